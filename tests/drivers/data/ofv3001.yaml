# pyvisa-sim model of the Polytec OFV-3001 S (OVD-01 velocity decoder, OVD-10 displacement).
# Like the real controller, a set command gives no answer (echo off) and an invalid setting
# changes nothing and answers nothing (no error response is defined), so the driver can only
# notice by reading the setting back.
spec: "1.1"
devices:
  ofv3001:
    eom:
      ASRL INSTR:
        q: "\n"
        r: "\n"
    dialogues:
      - q: "ECHOOFF"
      - q: "ECHOON"
      - q: "REN"
      - q: "GTL"
      - q: "LLO"
      - q: "RES"
      - q: "OVR"
        r: "0"
    properties:
      signal_level:
        # LEVSET is not the controller's: the tests' way to take the signal away
        default: 12
        getter:
          q: "LEV"
          r: "{:d}"
        setter:
          q: "LEVSET{:d}"
        specs:
          type: int
      velocity_range:
        default: 3
        getter:
          q: "VELO?"
          r: "{:d}"
        setter:
          q: "VELO{:d}"
        specs:
          valid: [1, 2, 3, 4, 5]
          type: int
      displacement_range:
        default: 5
        getter:
          q: "AMPL?"
          r: "{:d}"
        setter:
          q: "AMPL{:d}"
        specs:
          valid: [3, 4, 5, 6, 7]
          type: int
      tracking:
        default: 0
        getter:
          q: "TRACK?"
          r: "{:d}"
        setter:
          q: "TRACK{:d}"
        specs:
          valid: [0, 1]
          type: int
resources:
  ASRL1::INSTR:
    device: ofv3001
