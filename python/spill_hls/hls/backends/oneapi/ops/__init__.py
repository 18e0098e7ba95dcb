"""The schedule of each op on this backend, one module per op named after it (`schedule(ly)`)."""
