"""Sub-commands of the ``pkm`` console script (one module each: ``configure`` and ``run``)."""
