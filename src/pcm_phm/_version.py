"""The package version, in its own module so that every layer can read it without importing the
root package (``pcm_phm/__init__.py`` is the top layer: it lazily exposes the API)."""

__version__ = "0.1.0"
