"""Sub-commands of the ``symfall`` CLI, one module each (see :mod:`symfall.cli`)."""
