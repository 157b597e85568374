"""The batch layer: stages over the scenes of a run folder, the engine that runs them, the manifest."""
