"""Campaigns: thousands of seeded demo episodes on Ray, their failures named, and a
report of reliability with its confidence intervals.

One Ray task per episode, each in a fresh worker process (``max_calls=1``): nothing
mutable is shared between episodes, so each is reproducible alone from its seed with
the command its record gives (:func:`episode.replay_command`)."""

from rapidbaxter.campaign.episode import EpisodeSpec, replay_command, run_episode
from rapidbaxter.campaign.failures import FAILURE_MODES, classify
from rapidbaxter.campaign.report import build_report, wilson, write_report
from rapidbaxter.campaign.runner import CampaignOptions, run_campaign

__all__ = [
    "FAILURE_MODES",
    "CampaignOptions",
    "EpisodeSpec",
    "build_report",
    "classify",
    "replay_command",
    "run_campaign",
    "run_episode",
    "wilson",
    "write_report",
]
