"""acejax: batched JAX evaluation of ACE (spatial-inspection-guided active exploration)."""

__version__ = "0.1.0"
