"""Bundled tracks (thesis text format), found through importlib.resources."""
