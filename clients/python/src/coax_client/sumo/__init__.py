"""Coax driving SUMO: scenario 1 of SCENARIOS.md (``python -m coax_client.sumo``)."""
