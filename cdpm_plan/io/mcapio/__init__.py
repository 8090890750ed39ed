"""cdpm's MCAP plumbing, in the mcap package's own split: `records` (message schemas and their encodings),
`writer` (one file written), `reader` (one file read, every failure an InputError naming the file).

Used by plan.mcap (`cdpm_plan.io.mcap_log`) and the execution log (`cdpm_plan.rig.log`).
"""
