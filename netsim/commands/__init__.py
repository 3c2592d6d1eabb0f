"""Sub-commands of ``netsim``: one module each, discovered automatically.

A module provides ``register(subparsers)``; its handler takes the parsed args and
returns an exit code. Keep handlers thin: parse, call library functions, write outputs.
"""
