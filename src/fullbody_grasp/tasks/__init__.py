"""Features (phi) and reward terms of the paper, each a small pure function of batched tensors.

Conventions used throughout (the simulator scene follows warp/Newton):
- quaternions are (x, y, z, w), unit norm, shape (..., 4);
- the 6D rotation is the first two *columns* of the rotation matrix, [R[:, 0], R[:, 1]]
  (Zhou et al. 2019, "On the continuity of rotation representations"), shape (..., 6);
- world z is up; positions in metres, forces in newtons, masses in kg;
- every function takes a leading batch dimension (number of worlds) and returns per-world values.
"""
