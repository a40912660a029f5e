"""One module per CLI sub-command (see :mod:`catomenv.cli`)."""
