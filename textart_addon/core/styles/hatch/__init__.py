"""Isoparametric hatching (paper 001): Algorithm 1 coverage, visibility, strokes."""
