# Encoder self-attention replaced by point GHA with k = 6 neighbours per level (thesis 7.4.3).
_base_ = './3detr_simrooms_4096.py'
model = dict(encoder=dict(attention=dict(_delete_=True, type='GHA', k=6)))
