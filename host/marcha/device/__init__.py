"""Talking to a device: the host link's protocol definition (``protocol``, read from data/protocol.toml),
its codec (``codec``: payloads and frames) and client (``link``), the SITL firmware process
(``sitl``), serial ports (``ports``), the source's legacy servo stream (``legacy``) and walk logs
(``logs``: the CSV a walk writes; ``log_zmp``: the ZMP it played, its polygons and measured state;
``log_report``: their summary and plots).
Imports marcha.gait and marcha.model."""
