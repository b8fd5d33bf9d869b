"""Robustness campaigns: many scenarios run as Dask tasks, one Parquet shard per point.

* :mod:`~robofdc.campaign.design` -- grid / random designs from a TOML file
  (:func:`load_campaign`, :class:`CampaignSettings`, :data:`SWEEP_KEYS`);
* :mod:`~robofdc.campaign.tasks` -- one point -> simulate, observe, metrics, one shard
  written atomically (:func:`run_point`);
* :mod:`~robofdc.campaign.runner` -- resumable execution on a LocalCluster or an
  existing scheduler (:func:`run_campaign`);
* :mod:`~robofdc.campaign.results` -- ``campaign_metrics.json`` and figures
  (:func:`write_results`).

``docs/campaign.md`` describes the configuration, the files and the metrics.
"""

from robofdc.campaign.design import (SWEEP_KEYS, Campaign, CampaignSettings, Point,
                                     build_campaign, load_campaign, point_scenario)
from robofdc.campaign.results import aggregate, write_results
from robofdc.campaign.runner import run_campaign
from robofdc.campaign.tasks import run_point

__all__ = ["SWEEP_KEYS", "Campaign", "CampaignSettings", "Point", "aggregate",
           "build_campaign", "load_campaign", "point_scenario", "run_campaign", "run_point",
           "write_results"]

#: The ``[campaign]`` section (``robofdc config`` lists it; ``[sweep]`` is free-form).
CONFIG_SECTIONS = {"campaign": CampaignSettings}
