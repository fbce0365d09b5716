"""Figures of the emotion chapter(s); plotting code lives here so notebooks show only the idea."""
