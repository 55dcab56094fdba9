"""The sections of a compressor file, one module per subsystem (:mod:`..params` composes them).

Each section is a frozen dataclass whose fields are declared with
:func:`~compressor_vib_ros.model.schema.param` (unit, range, description) and whose ``check``
yields the problems that need more than one field. Positions are in the reference frame O_ref
(see :mod:`..params`).
"""
