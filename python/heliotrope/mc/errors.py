"""Errors of the campaign machinery."""

from __future__ import annotations


def config_error(problems: list[tuple[str, str]]) -> Exception:
    """A ``heliotrope.ConfigError`` listing ``problems`` (same form as the Rust readers')."""
    from heliotrope import ConfigError

    n = len(problems)
    msg = f"{n} problem{'' if n == 1 else 's'} in configuration:" + "".join(f"\n  {p}: {m}" for p, m in problems)
    err = ConfigError(msg)
    err.problems = list(problems)
    return err


class CampaignMismatch(ValueError):
    """``resume`` was asked for an output directory holding a different campaign, or a campaign
    directory already holds results and ``resume`` was not asked for."""


__all__ = ["CampaignMismatch", "config_error"]
