"""A training run: the lerobot-train output layout (local or on the Hub), how rtcn starts one, its log,
and the after-the-fact choice of its best checkpoint."""
