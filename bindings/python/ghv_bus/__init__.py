"""GHV bus bindings for Python peers.

`ghv_bus.messages` (generated from the Rust field tables) holds the payload structures,
services and codes; `ghv_bus.peer` (needs PyPI `iceoryx2`) implements the peer protocol of
bus-schema/README.md so a controller is one `step(measurement, reference) -> command`.
"""
