"""Baseline controllers for dp_gym (SB3-style policies)."""
