# The public AMoD city scenarios (MIT licence): file, sha256, public source and the
# calibration of the public meta-RL AMoD work (demand ratio, start hour, minutes per
# step, cost per vehicle-minute). The files are not shipped: tasks.av.cities looks
# them up in $AMOD_DATA, then the user's cache folder.

nyc_brooklyn:
  file: scenario_nyc_brooklyn.json
  sha256: 384b2fdfc023b66a1d88736ce216452a1a03753d908c386e806f8c025ef28bab
  source: https://github.com/DanieleGammelli/graph-rl-for-network-optimization
  calibration: {demand_ratio: 9, start_hour: 19, step_minutes: 4, cost_per_minute: 0.5}
nyc_man_middle:
  file: scenario_nyc_man_middle.json
  sha256: 2d681eef3069dd31aa7667014fe9ec04ebce0d8e62f0a01c0ef6f2ff45c5200d
  source: https://github.com/DanieleGammelli/graph-meta-rl-for-amod
  calibration: {demand_ratio: 1.8, start_hour: 19, step_minutes: 3, cost_per_minute: 0.5}
nyc_man_north:
  file: scenario_nyc_man_north.json
  sha256: c5ec096d56a40508e85afafb1e845acac6e652eb2ec9150637992ff14cdac0fd
  source: https://github.com/DanieleGammelli/graph-meta-rl-for-amod
  calibration: {demand_ratio: 1.8, start_hour: 19, step_minutes: 3, cost_per_minute: 0.5}
nyc_man_south:
  file: scenario_nyc_man_south.json
  sha256: 99994cd0da4beb833a873d8263dfc26aa34aa22684e85dacc2c7c4f2a5e08b58
  source: https://github.com/DanieleGammelli/graph-meta-rl-for-amod
  calibration: {demand_ratio: 1.8, start_hour: 19, step_minutes: 3, cost_per_minute: 0.5}
porto:
  file: scenario_porto.json
  sha256: 2ab57ff1d59cdfcb2ecaf7b06206750156f1b5409fd09cd05aa71f14d96cccdc
  source: https://github.com/DanieleGammelli/graph-meta-rl-for-amod
  calibration: {demand_ratio: 4, start_hour: 8, step_minutes: 3, cost_per_minute: 0.1}
rome:
  file: scenario_rome.json
  sha256: fb17038224349bf392a466e3ef3fdfc2f1ad108eea96119d1108cbd88db714c1
  source: https://github.com/DanieleGammelli/graph-meta-rl-for-amod
  calibration: {demand_ratio: 1.8, start_hour: 8, step_minutes: 3, cost_per_minute: 0.1}
san_francisco:
  file: scenario_san_francisco.json
  sha256: 632c9572f7e28aa33bfdf3c81b8863005b4c89a40833aac856e4b747e5fabf19
  source: https://github.com/DanieleGammelli/graph-meta-rl-for-amod
  calibration: {demand_ratio: 2, start_hour: 19, step_minutes: 3, cost_per_minute: 0.2}
shenzhen_downtown_east:
  file: scenario_shenzhen_downtown_east.json
  sha256: 18108c9b4ad1868ddc75bd4638ab710f7e26918c483a8a452e9966cefc767d9e
  source: https://github.com/DanieleGammelli/graph-meta-rl-for-amod
  calibration: {demand_ratio: 3, start_hour: 8, step_minutes: 3, cost_per_minute: 0.5}
shenzhen_downtown_west:
  file: scenario_shenzhen_downtown_west.json
  sha256: c867b2b0f2373b28657e4a87e3f603ae71771e5a8e36e0680d479fa6cfaeb1b5
  source: https://github.com/DanieleGammelli/graph-rl-for-network-optimization
  calibration: {demand_ratio: 2.5, start_hour: 8, step_minutes: 3, cost_per_minute: 0.5}
shenzhen_north:
  file: scenario_shenzhen_north.json
  sha256: 9475c8b6ab64f1411b3ee6cc1ebb2516c9123749c0dd07d08572cbde53d7ea50
  source: https://github.com/DanieleGammelli/graph-meta-rl-for-amod
  calibration: {demand_ratio: 3, start_hour: 8, step_minutes: 3, cost_per_minute: 0.5}
