"""Reports: the paper's tables as LaTeX (``tables``, ``latex``) and figures (``figures``)."""
