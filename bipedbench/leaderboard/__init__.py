"""Leaderboard submissions: pack a run (``submit``), check one without trusting it (``verify``).

A submission is a zip of ``submission.json`` (what was trained, how, and what it scored;
the schema is ``schema.json`` beside this file) and one actor per seed as safetensors.
Verifying never unpickles and never imports code from the archive: it checks the schema,
the sha256 of every file, the archive's size and paths, the tensors against the actor the
agent registry builds from the declared agent and config, and then re-evaluates every seed.
"""
