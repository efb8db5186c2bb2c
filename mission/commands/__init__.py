"""The ``mission`` commands: one module per command; ``common`` for what they share."""
