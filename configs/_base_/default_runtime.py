# Runtime defaults shared by every config: hooks, seeding, AMP, NaN handling, resume.
default_hooks = dict(
    logger=dict(type='LoggerHook', interval=10),  # tqdm bar + work_dir/log.jsonl every 10 iterations
    checkpoint=dict(type='CheckpointHook', interval=1, save_best='auto'),  # epoch_N / latest / best_<metric>
)
custom_hooks = []
seed = 0
deterministic = False
amp = False            # mixed precision (float16 autocast + GradScaler); used on CUDA only
grad_clip = None       # e.g. dict(max_norm=35.0)
nan_policy = 'raise'   # 'raise': stop at a non-finite loss; 'skip': skip that step
find_unused_parameters = False  # DistributedDataParallel option for models with conditional branches
sync_bn = False        # under torchrun on CUDA: convert BatchNorm layers to SyncBatchNorm
work_dir = None        # default: work_dirs/<config name>
load_from = None       # weights-only initialisation
resume = False         # True: continue from work_dir/latest.pth
