"""planning.spring."""
