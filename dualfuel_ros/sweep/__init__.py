"""Sweep files and many closed-loop scenarios on Dask."""
