"""The per-fingertip contact-map CVAE (GrainGrasp Section III-B)."""
