"""One module per reproducible paper figure (``catomenv reproduce figNN``)."""
