# Tab. 3 row 1: no decoupling (one full-body prior), one stage (object free), no target guidance.
variant: {decoupling: false, two_stage: false, target_guidance: false}
