"""The version of warpcat, in one place (``warpcat.__version__`` and the metadata of every output)."""

__version__ = "0.1.0"
