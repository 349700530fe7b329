"""The `rtcn` console script (`rtcn.cli.main:main`): one module per command group, each a thin layer of
flags over one library call. Every command module has `register(subparsers)`, which adds its parsers with
`rtcn.cli.flags.add_command` and sets `func` to a `handle_<command>(args)` function."""
