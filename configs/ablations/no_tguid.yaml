# Tab. 3 row 3: decoupling + two-stage training; no target guidance.
variant: {decoupling: true, two_stage: true, target_guidance: false}
