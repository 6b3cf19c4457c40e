"""Robots and planning problems."""
