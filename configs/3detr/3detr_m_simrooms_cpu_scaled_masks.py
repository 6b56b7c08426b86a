# 3detr_m_simrooms_cpu.py with its distance masks scaled to the CPU size's token spacing: 512 (256 after
# pooling) encoder tokens per room lie about twice as far apart as 3DETR-m's 2048 (1024), so radii of
# 0.32 / 1.28 / 2.88 m instead of 0.16 / 0.64 / 1.44 m reach about as many tokens as the full size's masks
# (docs/benchmarks.md, "3DETR-m: tokens within the distance masks").
_base_ = './3detr_m_simrooms_cpu.py'
model = dict(encoder=dict(attention=dict(mask_radius=[0.32, 1.28, 2.88])))
