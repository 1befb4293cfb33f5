"""Evaluation: the paper's metrics (``metrics``), their geometry (``geometry``), the phase split
(``phases``), Gaussian smoothing (``smoothing``), per-sequence scoring (``score``), the metrics
file layout (``results``) and the baselines' file format (``baselines``)."""
