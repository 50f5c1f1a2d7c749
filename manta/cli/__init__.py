"""The `manta` command line, one module per subcommand.

- `command`: the parser (subcommands from the `manta.commands` entry points) and `main(argv)`;
- `run`: `manta run MODEL.py` (one run: final states, metrics, a plot, a Rerun recording);
- `campaign`: `manta campaign MODEL.py` (a Monte-Carlo campaign on Dask);
- `errors`: `CommandError`, what a user fixes, printed in one line.

`fmu` (`manta fmu export`) and `bridge` (`manta sitl`) register their own subcommands the same
way, through the entry points. A MODEL.py is read by `manta.model_file`; the plot of a run is
`manta.view.plot`.
"""
from __future__ import annotations

from .errors import CommandError, user_errors
from .command import build_parser, main

__all__ = ["CommandError", "build_parser", "main", "user_errors"]
