"""The ``sss`` command and its subcommands: argument types, parsers, and one module per subcommand."""
