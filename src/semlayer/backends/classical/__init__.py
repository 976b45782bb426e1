"""The classical CPU backends: no learning, no weights, well under a second per icon."""
