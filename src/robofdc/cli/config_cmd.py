"""``robofdc config``: every configuration key with its unit, default and meaning."""

from __future__ import annotations

import argparse


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("config", help="list every configuration key with unit and default")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from robofdc.config import describe_schema
    from robofdc.experiments import full_schema
    print(describe_schema(full_schema()))
    return 0
