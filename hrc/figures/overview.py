"""Figures of the overview chapter(s); plotting code lives here so notebooks show only the idea."""
