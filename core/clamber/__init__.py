"""clamber: learned multi-contact navigation planning for humanoid robots."""
__version__ = "0.1.0"
