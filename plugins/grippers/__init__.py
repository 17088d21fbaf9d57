"""Built-in grippers plugins."""
