"""The paper's published numbers, quoted as data (never computed, never fed back in).

Source: *"An SVM-based neural adaptive variable structure observer for fault diagnosis
and fault-tolerant control of a robot manipulator"*, Sec. 4 (``paper/svm-anhvso-fdc-
puma.txt`` in the project's shared notes). Everything in this module is **quoted** from
the paper's text and tables, so that the report can put our measured numbers beside
them. Nothing here is an input of the pipeline.

* :data:`TABLE3` -- Table 3, SVM accuracy per class (%) for ANHVSO, NHVSO and VSO.
* :data:`TABLE4` -- Table 4, the literature observers' accuracy per class (%), as the
  paper reports them (values of other publications, not re-run by the paper or by us).
* :data:`FTC_DEVIATION_RAD` -- Figs. 9-11 text: the joint-position difference between
  normal and faulty runs under AMFBVSC, rad.
"""

from __future__ import annotations

from types import MappingProxyType
from typing import Mapping

#: Class keys, in the paper's row order (our ``robofdc.faults.CLASSES`` plus "average").
ROWS: tuple[str, ...] = ("normal", "actuator", "sensor", "actuator-sensor", "average")

#: Where each quoted block comes from.
SOURCE: Mapping[str, str] = MappingProxyType({
    "table3": "paper Table 3 (Sec. 4.2): fault diagnosis results, SVM + ANHVSO/NHVSO/VSO",
    "table4": "paper Table 4 (Sec. 4.2): values of other publications as the paper quotes "
              "them (refs. [2], [8], [10], [29], [30]); not re-run by the paper or by us",
    "ftc": "paper Sec. 4.3, text on Figs. 9-11: normal - faulty joint-position difference "
           "with AMFBVSC",
})


def _ro(d: dict) -> Mapping:
    return MappingProxyType({k: MappingProxyType(v) if isinstance(v, dict) else v
                             for k, v in d.items()})


#: Paper Table 3, accuracy in % per class (quoted).
TABLE3: Mapping[str, Mapping[str, float]] = _ro({
    "ANHVSO": {"normal": 100.0, "actuator": 97.4, "sensor": 99.1, "actuator-sensor": 98.3,
               "average": 98.7},
    "NHVSO": {"normal": 95.7, "actuator": 72.4, "sensor": 55.2, "actuator-sensor": 63.8,
              "average": 71.7},
    "VSO": {"normal": 96.6, "actuator": 60.0, "sensor": 59.5, "actuator-sensor": 62.1,
            "average": 69.5},
})

#: Full names of the literature observers of Table 4 and the paper's reference numbers.
TABLE4_NAMES: Mapping[str, str] = MappingProxyType({
    "ALFPIDO": "ARX-Laguerre fuzzy PID observer [2]",
    "FALFEFLO": "fuzzy ARX-Laguerre fuzzy extended feedback linearization observer [8]",
    "ALFEPIO": "ARX-Laguerre fuzzy extended PI observer [10]",
    "FPIFLO": "fuzzy PI feedback linearization observer [29]",
    "ALEPIO": "ARX-Laguerre extended PI observer [30]",
})

#: Paper Table 4, accuracy in % per class of the literature observers (quoted).
TABLE4: Mapping[str, Mapping[str, float]] = _ro({
    "ALFPIDO": {"normal": 94.8, "actuator": 91.1, "sensor": 73.8, "actuator-sensor": 82.4,
                "average": 85.5},
    "FALFEFLO": {"normal": 97.4, "actuator": 94.0, "sensor": 91.6, "actuator-sensor": 89.8,
                 "average": 93.2},
    "ALFEPIO": {"normal": 96.1, "actuator": 92.0, "sensor": 86.7, "actuator-sensor": 89.0,
                "average": 90.9},
    "FPIFLO": {"normal": 91.0, "actuator": 89.2, "sensor": 74.2, "actuator-sensor": 88.0,
               "average": 85.6},
    "ALEPIO": {"normal": 88.0, "actuator": 86.0, "sensor": 70.2, "actuator-sensor": 88.2,
               "average": 83.1},
})

#: Paper Figs. 9-11: |q_normal - q_faulty| with AMFBVSC, rad (the text gives "about"
#: values, read off the figures; the figures' axes carry no unit, rad is assumed).
FTC_DEVIATION_RAD: Mapping[str, float] = MappingProxyType({
    "actuator": 0.2e-3, "sensor": 1e-3, "actuator-sensor": 0.25e-3})

#: The paper's figure number of each FTC deviation.
FTC_FIGURE: Mapping[str, int] = MappingProxyType({
    "actuator": 9, "sensor": 10, "actuator-sensor": 11})

#: Paper's claim of Figs. 9-11: AMFBVSC deviates less than FBVSC and BVSC.
FTC_ORDER_CLAIM: tuple[str, ...] = ("AMFBVSC", "FBVSC", "BVSC")


def as_json() -> dict:
    """All quoted values as plain JSON-ready data, each block marked ``"quoted": True``."""
    return {
        "quoted": True,
        "source": dict(SOURCE),
        "table3_percent": {k: dict(v) for k, v in TABLE3.items()},
        "table4_percent": {k: dict(v) for k, v in TABLE4.items()},
        "table4_names": dict(TABLE4_NAMES),
        "ftc_deviation_rad": dict(FTC_DEVIATION_RAD),
        "ftc_order_claim": list(FTC_ORDER_CLAIM),
    }
