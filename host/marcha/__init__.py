"""marcha: host tool and double-precision reference for the marcha biped firmware."""

__version__ = "0.1.0"
