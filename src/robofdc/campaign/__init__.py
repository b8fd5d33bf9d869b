"""Robustness campaigns: many scenarios run as Dask tasks, one Parquet shard per point.

* :mod:`~robofdc.campaign.design` -- grid / random designs from a TOML file
  (:func:`load_campaign`, :class:`CampaignSettings`, :data:`SWEEP_KEYS`);
* :mod:`~robofdc.campaign.tasks` -- one point -> simulate, observe, metrics, one shard
  written atomically (:func:`run_point`);
* :mod:`~robofdc.campaign.runner` -- resumable execution on a LocalCluster or an
  existing scheduler (:func:`run_campaign`);
* :mod:`~robofdc.campaign.results` -- ``campaign_metrics.json`` and figures
  (:func:`write_results`);
* control campaigns (``[campaign] kind = "control"``): the fault-tolerant controllers at
  every point -- :mod:`~robofdc.campaign.control_design` (``[control_campaign]``,
  :class:`ControlCampaignSettings`), :mod:`~robofdc.campaign.control_tasks` (one point
  -> one shard, :func:`run_control_point`), :mod:`~robofdc.campaign.control_results`
  (the order of the controllers, ``control_campaign_metrics.json`` and the robustness
  figure, :func:`write_control_results`).

``docs/campaign.md`` describes the configuration, the files and the metrics.
"""

from robofdc.campaign.control_design import ControlCampaignSettings
from robofdc.campaign.control_results import aggregate_control, write_control_results
from robofdc.campaign.control_tasks import run_control_point
from robofdc.campaign.design import (SWEEP_KEYS, Campaign, CampaignSettings, Point,
                                     build_campaign, load_campaign, point_scenario)
from robofdc.campaign.results import aggregate, write_results
from robofdc.campaign.runner import run_campaign
from robofdc.campaign.tasks import run_point

__all__ = ["SWEEP_KEYS", "Campaign", "CampaignSettings", "ControlCampaignSettings", "Point",
           "aggregate", "aggregate_control", "build_campaign", "load_campaign",
           "point_scenario", "run_campaign", "run_control_point", "run_point",
           "write_control_results", "write_results"]

#: The ``[campaign]`` and ``[control_campaign]`` sections (``robofdc config`` lists them;
#: ``[sweep]`` is free-form).
CONFIG_SECTIONS = {"campaign": CampaignSettings, "control_campaign": ControlCampaignSettings}
