"""planning.catch."""
