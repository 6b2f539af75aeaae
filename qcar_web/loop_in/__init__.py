"""The exported controller in the loop (``docs/loop_in.md``, ``docs/protocol.md``): the frame
protocol (:mod:`.protocol`), byte transports (:mod:`.transport`), the bed one sample at a time
(:mod:`.bed`), software in the loop (:mod:`.sil`), hardware in the loop (:mod:`.hil`), the
sketch built against a board stub (:mod:`.board`) and a Python board emulator with injected
faults (:mod:`.emulator`).  No Dash here."""
