"""Per-fingertip contact maps: annotation from a posed hand and a geometric proposer."""
