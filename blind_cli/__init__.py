"""blind: motion planning in a partly sensed workspace by Bayesian learning from critiques (BLIND)."""

__version__ = "0.1.0"
