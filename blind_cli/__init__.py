"""blind: motion planning in a partly sensed workspace by Bayesian learning from critiques (BLIND)."""

from blind_cli.cache import configure_kernel_cache

__version__ = "0.1.0"

configure_kernel_cache()
