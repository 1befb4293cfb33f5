# Tab. 3 row 2: decoupled hand and body priors; one stage; no target guidance.
variant: {decoupling: true, two_stage: false, target_guidance: false}
