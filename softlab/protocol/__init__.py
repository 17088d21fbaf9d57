"""The protocol language: its schema, the loader that keeps line numbers, and schedule expansion."""
