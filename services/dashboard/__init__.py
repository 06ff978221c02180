"""The web dashboard: watch the live system and teach it by hand from a browser.

`live.LiveView` keeps what the page shows up to date from the bus, `queries` asks the
learners what they say of themselves, `learners.LearnerPanel` keeps their rows between
rounds (stale, not gone, when a learner does not answer), `hand_tutor.HandTutor` turns
held keys into human tutor messages, `server` serves the page, its pushed events and its
JSON API (on 127.0.0.1 unless configured otherwise), and `python -m services.dashboard`
(or `alex dashboard`) runs it.
"""
