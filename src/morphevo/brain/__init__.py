"""The brain: a network of coupled Hopf oscillators (paper Eq. 1, 2) and the IMU sensory signal (Eq. 3)."""
