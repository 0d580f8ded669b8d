"""Planning: the stages that turn a scenario into a flown path (search, smoothing) and the
Plan they produce."""
