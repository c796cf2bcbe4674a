"""RPLAN readers and the raster-to-vector pipeline (python -m data_prep)."""
