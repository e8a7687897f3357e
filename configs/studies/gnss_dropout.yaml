# How long a GNSS outage can the mapper afford? The serpentine drive (two corridors, a U-turn and
# the return along the headland, 205 s) with every fix, with none, and with one outage of 10, 20,
# 40, 80 or 160 s starting 30 s in (after GNSS has placed the map).
#   slam compare configs/studies/gnss_dropout.yaml --out studies/dropout/
name: GNSS dropout
description: Outages of increasing length on the serpentine drive in high vegetation.
bags:
  - {name: serpentine_high, simulate: ../simulator/serpentine_high.yaml}
filters: [none]
gnss:
  - all
  - none
  - {name: outage, outages: [10, 20, 40, 80, 160], outage_start: 30}
