"""Sub-commands of the ``rled-control`` command line, one module each."""
