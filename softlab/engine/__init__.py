"""The run engine: the trial loop and its states, TrialContext, fixed-rate control loops, documents and the bus."""
