"""Geometry shared by hand models and evaluation: inside tests, distances."""
