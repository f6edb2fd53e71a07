"""Bundled coaster styles (TOML), found through importlib.resources."""
