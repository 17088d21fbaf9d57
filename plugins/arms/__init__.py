"""Built-in arms plugins."""
