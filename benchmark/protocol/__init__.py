"""The protocol of a run: conditions, config, feedback schedule, seeds, presets, builders."""
