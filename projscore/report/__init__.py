"""Figures, tables and the report: the only place where matplotlib is used."""
