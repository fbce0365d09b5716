"""Figures of the human chapter(s); plotting code lives here so notebooks show only the idea."""
