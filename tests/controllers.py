"""Controller files for the closed-loop tests: SISO and MIMO, continuous
and digital, with and without feed-through and delay (TOML text; u = K y)."""

CONTROLLERS = {
    # a static gain: only the algebraic loop through the plant's D and the controller's D
    "static": """
[controller]
inputs = ["tei"]
outputs = ["te_cmd"]
A = []
B = []
C = []
D = [[-0.02]]
""",
    "mimo": """
[controller]
inputs = ["tei", "teo", "pitch"]
outputs = ["te_cmd", "us_cmd"]
A = [[-8.0, 3.0], [-3.0, -8.0]]
B = [[1.0, -0.5, 2.0], [0.3, 1.0, -1.0]]
C = [[-0.04, 0.01], [0.02, 0.03]]
D = [[-0.01, 0.004, 0.05], [0.002, -0.003, 0.0]]
""",
    "digital-delay": """
[controller]
inputs = ["tei"]
outputs = ["te_cmd"]
A = [[0.9]]
B = [[1.0]]
C = [[-0.004]]
D = [[-0.01]]
dt = 0.005
delay_samples = 1
""",
    # digital with feed-through and no delay: the algebraic loop at the samples
    "digital-mimo": """
[controller]
inputs = ["tei", "leo"]
outputs = ["te_cmd", "us_cmd"]
A = [[0.8, 0.1], [-0.1, 0.7]]
B = [[1.0, 0.0], [0.0, 1.0]]
C = [[-0.005, 0.002], [0.001, 0.003]]
D = [[-0.015, 0.0], [0.0, 0.01]]
dt = 0.01
""",
    "digital-static-delay": """
[controller]
inputs = ["teo"]
outputs = ["us_cmd"]
A = []
B = []
C = []
D = [[0.05]]
dt = 0.004
delay_samples = 2
""",
}


def write(folder, name: str):
    """The controller ``name`` written as ``folder/name.toml``; returns the path."""
    path = folder / f"{name}.toml"
    path.write_text(CONTROLLERS[name])
    return path
