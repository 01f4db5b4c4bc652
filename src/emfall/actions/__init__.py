"""Alert delivery: the durable outbox and the sinks (MQTT, webhook, console).

``AlertOutbox`` (SQLite, WAL) stores each alert before any delivery; ``AlertDispatcher``
delivers the outbox's alerts through the sinks at least once, in order, with backoff across
restarts. Payloads carry a unique ``alert_id`` for de-duplication (``alert_payload``).
This stage imports only ``emfall.types``, ``config``, ``geometry`` and ``errors``.
"""

from emfall.actions.dispatcher import AlertDispatcher, retry_delay_s
from emfall.actions.outbox import AlertOutbox, PendingDelivery
from emfall.actions.payload import ALERT_KINDS, alert_payload, encode_payload
from emfall.actions.sink import AlertSink, ConsoleAlertSink
from emfall.actions.webhook import WebhookAlertSink, sign_body

__all__ = [
    "ALERT_KINDS",
    "AlertDispatcher",
    "AlertOutbox",
    "AlertSink",
    "ConsoleAlertSink",
    "PendingDelivery",
    "WebhookAlertSink",
    "alert_payload",
    "encode_payload",
    "retry_delay_s",
    "sign_body",
]
