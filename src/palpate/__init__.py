"""palpate: stiffness imaging with a soft continuum probe."""

__version__ = "0.1.0"
