"""The web dashboard: watch the live system and teach it by hand from a browser.

`live.LiveView` keeps what the page shows up to date from the bus, `hand.HandTutor`
turns held keys into human tutor messages, `server` serves the page and its JSON API
(on 127.0.0.1 unless configured otherwise), and `python -m services.dashboard` (or
`alex dashboard`) runs it.
"""
