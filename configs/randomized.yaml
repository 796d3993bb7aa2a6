# Domain randomisation on (tqbot_drake.scenario.DomainRandomization's ranges): per episode the
# feet's friction and a payload on the middle segment; per env the leg PD strength and the
# command latency.
randomization: {enabled: true}
