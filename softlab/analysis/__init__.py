"""Analysis of recorded runs: success tables (tables.py), statistics (stats.py), smoothness (sparc.py)."""
