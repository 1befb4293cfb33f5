# Tab. 3 row 4: the full method (decoupling + two-stage + target guidance).
variant: {decoupling: true, two_stage: true, target_guidance: true}
