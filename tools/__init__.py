"""Scripts and offline tools: the codec fuzzer, the estimators' offline evaluation and its
truth trajectories.  Not installed with the packages; run from the repository root
(``python -m tools.offline_eval``, ``python tools/fuzz_codecs.py``), and importable from the tests.
"""
