"""The batched trainer: N SAC agents in one set of tensors, stepped and updated together."""
