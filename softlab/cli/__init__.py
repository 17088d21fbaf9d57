"""The command line: a typer app whose commands are imported only when invoked."""
