"""Helpers the test files share (exposed to them by conftest.py, which puts tests/ on sys.path)."""
