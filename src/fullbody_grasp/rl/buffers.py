"""A fixed-size ring buffer of flat samples, for demo (s, s') pairs and replayed policy pairs."""
from __future__ import annotations

import torch


class RingBuffer:
    """Keeps the newest ``capacity`` rows; ``sample`` draws uniformly with replacement."""

    def __init__(self, capacity: int, dim: int, device="cpu"):
        if capacity <= 0:
            raise ValueError(f"RingBuffer: capacity must be > 0 (config *_buffer_size), got {capacity}")
        self.data = torch.zeros(capacity, dim, device=device)
        self.capacity, self.size, self.head = capacity, 0, 0

    def push(self, x: torch.Tensor) -> None:
        x = x.reshape(-1, self.data.shape[1])[-self.capacity:]
        n = x.shape[0]
        idx = (self.head + torch.arange(n, device=self.data.device)) % self.capacity
        self.data[idx] = x.to(self.data.device, self.data.dtype)
        self.head = (self.head + n) % self.capacity
        self.size = min(self.size + n, self.capacity)

    def sample(self, n: int, generator: torch.Generator | None = None) -> torch.Tensor:
        if self.size == 0:
            raise RuntimeError("RingBuffer.sample: buffer is empty (fill it before training the discriminator)")
        idx = torch.randint(0, self.size, (n,), device=self.data.device, generator=generator)
        return self.data[idx]
