"""Tests of rled-control."""
