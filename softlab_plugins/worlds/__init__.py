"""Built-in worlds plugins."""
