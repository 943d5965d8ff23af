"""Control side of coland: pure numpy controllers, batched over agents (no jsbsim here)."""
