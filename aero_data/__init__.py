"""The shipped aerodynamic tables, their generator (``generate_default.py``) and variant tables (``variants.py``)."""
