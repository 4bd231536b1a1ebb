"""Thesis chapter 6 across runs (see the modules)."""
