"""lipphys: executable reproduction of Basu, Oliver & Pentland's physically-based lip model."""

__version__ = "0.1.0"
