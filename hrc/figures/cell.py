"""Figures of the cell chapter(s); plotting code lives here so notebooks show only the idea."""
