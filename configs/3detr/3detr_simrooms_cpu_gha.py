# 3detr_simrooms_cpu.py with the encoder self-attention replaced by point GHA, k = 6 neighbours per level.
_base_ = './3detr_simrooms_cpu.py'
model = dict(encoder=dict(attention=dict(_delete_=True, type='GHA', k=6)))
