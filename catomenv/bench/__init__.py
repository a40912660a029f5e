"""One module per benchmark (``catomenv bench NAME``)."""
