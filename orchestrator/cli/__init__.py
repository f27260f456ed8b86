"""The command line, ``python -m orchestrator COMMAND`` or ``sftc COMMAND``: the parser and the dispatch
(:mod:`.parser`), and the commands grouped by what they do: running and plotting (:mod:`.run`),
analyses and campaigns (:mod:`.analyses`), other tools (:mod:`.interop`) and maintenance of the
project's files (:mod:`.maintenance`). Each command imports what it needs when it runs.
"""
from .parser import build_parser, main

__all__ = ["build_parser", "main"]
