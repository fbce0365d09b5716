"""Figures of the mpc chapter(s); plotting code lives here so notebooks show only the idea."""
