"""SMPL-X body model: loading the user's file through smplx, or a synthetic stand-in in its format."""
