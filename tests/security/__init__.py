"""The threat model of SECURITY.md, one file per threat: a results folder is untrusted."""
