"""The simulated human's channels (wheel, head) and the encodings of their feedback."""
