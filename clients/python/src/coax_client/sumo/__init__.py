"""Coax driving SUMO: the paper's scenario 1 (``python -m coax_client.sumo``)."""
