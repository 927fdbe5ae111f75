"""The grasp-success classifier behind E_net (GrainGrasp Section IV-A)."""
