"""Safe reading of untrusted input files."""
