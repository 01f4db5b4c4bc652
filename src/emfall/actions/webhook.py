"""Webhook sink: each alert as an HTTP POST of its JSON, signed with HMAC-SHA256.

Headers: ``Content-Type: application/json``, ``X-Emfall-Alert-Id`` (de-duplicate on it) and,
when a key is set, ``X-Emfall-Signature: sha256=<hex>`` — the HMAC-SHA256 of the exact body
bytes under the shared key. A receiver recomputes it over the raw body and compares with
``hmac.compare_digest``; the payload's ``time`` lets it refuse replays. Any 2xx answer is a
delivery; anything else (other status, timeout, refused connection) raises
:class:`~emfall.errors.DeliveryError` and the dispatcher retries with backoff.
"""

from __future__ import annotations

import hashlib
import hmac
import urllib.error
import urllib.request
from typing import Any

from emfall.actions.payload import encode_payload
from emfall.errors import DeliveryError

__all__ = ["SIGNATURE_HEADER", "WebhookAlertSink", "sign_body"]

SIGNATURE_HEADER = "X-Emfall-Signature"


def sign_body(body: bytes, key: bytes) -> str:
    """The signature header's value for ``body``: ``sha256=<hex digest>``."""
    return "sha256=" + hmac.new(key, body, hashlib.sha256).hexdigest()


class WebhookAlertSink:
    """POST alerts to ``url``.

    Parameters
    ----------
    url
        ``http://`` or ``https://`` endpoint.
    secret
        HMAC key (bytes); empty = unsigned.
    timeout_s
        Seconds to wait for the answer.
    name
        Sink name in the outbox (``"webhook"``).
    """

    def __init__(
        self, url: str, *, secret: bytes = b"", timeout_s: float = 5.0, name: str = "webhook"
    ) -> None:
        if not url.startswith(("http://", "https://")):
            raise ValueError(f"webhook URL must be http:// or https://; got {url!r}")
        self.url = url
        self.name = name
        self._secret = secret
        self._timeout_s = timeout_s

    def deliver(self, payload: dict[str, Any]) -> None:
        body = encode_payload(payload)
        headers = {
            "Content-Type": "application/json",
            "User-Agent": "emfall",
            "X-Emfall-Alert-Id": str(payload["alert_id"]),
        }
        if self._secret:
            headers[SIGNATURE_HEADER] = sign_body(body, self._secret)
        request = urllib.request.Request(self.url, data=body, headers=headers, method="POST")
        try:
            with urllib.request.urlopen(request, timeout=self._timeout_s) as answer:
                status = int(answer.status)
        except urllib.error.HTTPError as exc:
            raise DeliveryError(f"webhook {self.url} answered HTTP {exc.code}") from None
        except (urllib.error.URLError, OSError, TimeoutError) as exc:
            reason = getattr(exc, "reason", exc)
            raise DeliveryError(f"webhook {self.url} unreachable: {reason}") from None
        if not 200 <= status < 300:
            raise DeliveryError(f"webhook {self.url} answered HTTP {status}")

    def publish_event(self, event: dict[str, Any]) -> None:
        return None

    def publish_status(self, status: dict[str, Any]) -> None:
        return None

    def close(self) -> None:
        return None
