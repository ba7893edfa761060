"""Beacon identification: codes, aliasing, the frequency planner, and the decoders."""

from optiloc.ids.alias import PAPER_FIG4, Fig4Fit, alias_bin, alias_frequency, fit_paper_fig4
from optiloc.ids.codes import COLOURS, SCHEMES, Code, assign_codes, capacity, code_table, enumerate_codes
from optiloc.ids.planner import DEFAULT_FLICKER_FLOOR_HZ, Plan, PlanError, plan_frequencies, plan_from_codes
from optiloc.ids.rolling import (
    StripeDecode,
    StripeMeasure,
    decode_stripes,
    measure_stripes,
    stripe_profile,
    stripe_spot,
)
from optiloc.ids.temporal import Decode, DecodeStatus, decode_series, simulate_series

__all__ = [
    "COLOURS",
    "DEFAULT_FLICKER_FLOOR_HZ",
    "PAPER_FIG4",
    "SCHEMES",
    "Code",
    "Decode",
    "DecodeStatus",
    "Fig4Fit",
    "Plan",
    "PlanError",
    "StripeDecode",
    "StripeMeasure",
    "alias_bin",
    "alias_frequency",
    "assign_codes",
    "capacity",
    "code_table",
    "decode_series",
    "decode_stripes",
    "enumerate_codes",
    "fit_paper_fig4",
    "measure_stripes",
    "plan_frequencies",
    "plan_from_codes",
    "simulate_series",
    "stripe_profile",
    "stripe_spot",
]
