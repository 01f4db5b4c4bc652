"""The online runtime behind ``emfall run``: sources, the loop, status, the web page.

Sits above the stages like :mod:`emfall.pipeline` (only the CLI imports it):
:mod:`~emfall.runtime.sources` (serial / sim / replay), :mod:`~emfall.runtime.loop` (the
bounded-latency loop), :mod:`~emfall.runtime.app` (assembly from ``[runtime]`` and
``[alerts]``, signals), :mod:`~emfall.runtime.web` (caregivers' page),
:mod:`~emfall.runtime.watch` (``emfall alerts watch``). See docs/runtime.md.
"""
