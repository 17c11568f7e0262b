"""Helpers the benchmarks share: RESULTS.md sections, SB3's TD3 protocol, isolated updates."""
