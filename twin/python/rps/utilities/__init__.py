"""The testbed simulator's utilities, in the API generation of this process."""
