"""What runs leave on disk: records, run files, provenance, policies, transitions, datasets."""
