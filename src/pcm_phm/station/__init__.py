"""The fleet ground station: every flight's records in, every filter's state and a replacement
plan out (``pcm-phm fleet``, :mod:`pcm_phm.api.station`; docs/station.md).

One module a concern: :mod:`~pcm_phm.station.config` (the store's settings),
:mod:`~pcm_phm.station.records` (the two record formats, the monitored samples),
:mod:`~pcm_phm.station.store` (the folder and its SQLite tables),
:mod:`~pcm_phm.station.prior` (learnt once at ``init``), :mod:`~pcm_phm.station.units` (the
register and the replacement log), :mod:`~pcm_phm.station.ingest`,
:mod:`~pcm_phm.station.engine` (one element's persisted monitor and its status),
:mod:`~pcm_phm.station.update` (every element with new records, on any executor),
:mod:`~pcm_phm.station.plan` (the fleet table, the plan), :mod:`~pcm_phm.station.dashboard`
(the web page) and :mod:`~pcm_phm.station.fleetsim` (a simulated fleet's records).
"""
