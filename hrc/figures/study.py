"""Figures of the study chapter(s); plotting code lives here so notebooks show only the idea."""
