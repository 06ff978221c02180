"""What `alex record` subscribes to."""

from __future__ import annotations


def test_without_frames_the_default_keys_leave_the_camera_out_of_the_subscriptions():
    from services.recorder.record import subscriptions

    keys = subscriptions("alex", "alex/**", frames=False)
    assert "alex/signal/*" in keys and "alex/world/truth" in keys
    assert not any("camera" in k or "**" in k for k in keys)
    assert subscriptions("alex", "alex/**", frames=True) == ["alex/**"]
    assert subscriptions("alex", "alex/signal/*", frames=False) == ["alex/signal/*"]
