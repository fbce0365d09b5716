"""Figures of the paths chapter(s); plotting code lives here so notebooks show only the idea."""
