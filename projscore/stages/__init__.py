"""Stage runners: load one scene's artifacts, call the core, write its artifacts (used by the batch engine)."""
