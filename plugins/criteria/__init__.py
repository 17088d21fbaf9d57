"""Built-in criteria plugins."""
