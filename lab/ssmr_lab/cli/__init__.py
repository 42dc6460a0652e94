"""The lab's sub-commands of ``ssmr``, each a ``register(subparsers)`` named in lab/setup.py."""
