"""What the toolkit needs from the operating system and from files it did not write.

Trusted caches (:mod:`~rled_control.support.cache_trust`: a cache entry that another user
owns or could write is never loaded), bounded YAML (:mod:`~rled_control.support.safe_yaml`:
alias bombs refused at load), held stop signals (:mod:`~rled_control.support.interrupts`:
Ctrl-C / SIGTERM wait while a complete record is written) and atomic writes
(:mod:`~rled_control.support.atomic_files`: no cut-short file on a full disk). The bottom
layer: it imports only :mod:`rled_control.errors`.
"""
