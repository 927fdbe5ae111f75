"""DCoG: Directional Consistency optimization for Grasping (GrainGrasp, Section IV)."""
