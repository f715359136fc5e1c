"""Hydra presets of the traversability plugin (found through ``clamber_config_searchpath``)."""
