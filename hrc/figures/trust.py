"""Figures of the trust chapter(s); plotting code lives here so notebooks show only the idea."""
