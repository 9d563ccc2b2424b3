"""sarmission: maritime search-and-rescue coverage missions for fixed-wing aircraft."""

__version__ = "0.1.0"
