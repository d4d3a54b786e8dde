"""Training one run or a batch of runs: SB3 with feedback, and the batched trainer."""
