"""What a results folder found: per-episode metrics, behaviour, paired differences, claims, tables and
figures. Functions of stored results that return frames and figures (``figures.save_figure`` writes
them); they read the store but never run a cell."""
