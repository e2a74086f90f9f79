"""Exact gradients of the closed loop's cost with respect to the controller's parameters
(docs/design.md#exact-gradients)."""
