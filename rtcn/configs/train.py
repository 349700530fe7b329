"""`rtcn train`'s loss choices: the tcn policy's time-contrastive losses (its `tcn_loss`, checked by
rtcn.policies.tcn.configuration_tcn) and the regression-only baseline (rtcn.runs.train.TrainJob)."""

TCN_LOSSES: tuple[str, ...] = ("triplet", "mv_triplet", "npairs")
# "supervised" is the regression-only baseline (tcn_weight 0: one frame per sample, no contrastive term).
LOSSES: tuple[str, ...] = (*TCN_LOSSES, "supervised")
