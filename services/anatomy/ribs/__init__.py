"""The skeletal layer: thorax frame, rib cage, ribs on the skin, tubes, exam points."""
