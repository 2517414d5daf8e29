"""Flutter under parameter uncertainty: samples from a CSV file or from
stated distributions (``distributions``), the batched flutter solve per
sample and its statistics (``montecarlo``), figures (``plots``)."""
