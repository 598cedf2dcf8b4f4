"""Sub-commands of the ``sharpfront`` CLI, one module each (see :mod:`sharpfront.cli`)."""
