"""The gait: its parameters (``params``: the definition data/params.toml, validation; ``paramfile``:
parameter files with their [gait], [ga] and [app] tables) and the reference it samples instant by
instant (``reference``: footprints, hip, ZMP reference; ``human``: the human joint data and the
joint map; ``polygon``: support polygons; ``human_pose``: the unoptimized pose and the joint map's
fit). Imports marcha.model only."""
