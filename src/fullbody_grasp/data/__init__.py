"""Data: the GRAB reader/writer (``grab``), procedural objects (``objects``), the synthetic
GRAB-format generator (``synthetic``), the test splits (``splits``) and the paper's
preprocessing (``preprocess*``)."""
