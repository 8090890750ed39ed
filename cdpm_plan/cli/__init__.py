"""The `cdpm` command line: a thin layer over the library."""
