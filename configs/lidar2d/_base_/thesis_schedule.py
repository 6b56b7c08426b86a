# Thesis training setup for DROW / DR-SPAAM: batch 8, Adam lr 1e-3 decayed exponentially to 1e-6, 40 epochs.
_base_ = '../../_base_/schedules/adam_expdecay_40e.py'
