"""Synthetic homes with exact ground truth, written in the native dataset layouts."""
