"""acejax.policy: ACE's frontier decision core, pure JAX (paper §IV-C, §IV-D, Algorithm 1).

- ``params``: ACEParams, the per-slot array form of ACEConfig (hyperparameters and switches).
- ``prospective``: U_base (Eq. 20).
- ``rejection``: r̃ (Eq. 23) and visual frontier rejection (Eq. 24).
- ``progress``: φ_R, L, Δ, χ and P_prog (Eq. 27-30).
- ``selection``: regulated utility U (Eq. 26, 31) and the argmax.
- ``decision``: FrontierInputs, Decision, ``decide`` / ``record_outcome`` (Algorithm 1
  lines 10-24) and their jitted, vmapped batch forms.
"""
