"""The deploy guide's complete program (docs/guides/deploy-in-c.md) compiles as the guide says and computes the
controller's tau_i as the Python FMU does at the same inputs."""
import re
import shutil
import subprocess

import numpy as np

GUIDE = "docs/guides/deploy-in-c.md"
STEPS = 300


def _guide(root):
    """``(main.c, the build-and-run commands)`` as the guide shows them."""
    text = (root / GUIDE).read_text()
    program = re.search(r"^```c\n(.*?)\n```$", text, flags=re.S | re.M).group(1) + "\n"
    block = text.split("Build and run it next to the FMU's sources:", 1)[1].split("\n\n")[1]
    commands = [line[4:] for line in block.splitlines() if line.startswith("    ")]
    return program, commands


def _python_tau_i(fmu_path, steps):
    """tau_i of the Python FMU controller_maccepa at the inputs main.c sets, in main.c's calling order
    (set the inputs at t, get tau_i, doStep from t)."""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    md = read_model_description(str(fmu_path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    folder = extract(str(fmu_path))
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=folder, modelIdentifier=md.coSimulation.modelIdentifier,
                    instanceName="controller")
    names = ["phi_o_d", "dphi_o_d", "phi_o", "phi_i", "dphi_o", "dphi_i", "P_hat", "k_s_hat"]
    refs = [vr[n] for n in names]
    h, out = 1e-3, []
    try:
        fmu.instantiate()
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
        for k in range(steps):
            t = k * h
            phi_o_d = 0.5 * t
            phi_o = phi_o_d - 0.01
            phi_i = phi_o + 0.02
            fmu.setReal(refs, [phi_o_d, 0.5, phi_o, phi_i, 0.4, 0.6, 0.0038 - 1e-6 * k, 191.0 - 0.05 * k])
            out.append((t, fmu.getReal([vr["tau_i"]])[0]))
            fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)
        fmu.terminate()
    finally:
        fmu.freeInstance()
        shutil.rmtree(folder, ignore_errors=True)
    return np.array(out)


def test_deploy_guide_program_computes_the_python_fmus_tau_i(root, built_fmus, tmp_path):
    """main.c from the guide, built with the guide's commands (cc, the FMU's sources/ unzipped), run for 300 steps
    of 1 ms: every (t, tau_i) it prints equals the Python FMU's bit for bit (the native controller is
    bit-identical to it, tests/fmus/test_native_components.py), and tau_i moves (3.37 N m at t = 0, then up, as the
    ramp in the reference and the falling P_hat, k_s_hat ask)."""
    from fmu_build.native import find_compiler
    from capabilities import require

    if find_compiler() is None or "controller_maccepa_c" not in built_fmus:
        require("cc", "no C compiler: the deploy guide's program cannot be built")
    program, commands = _guide(root)
    assert len(commands) == 3 and commands[0].startswith("unzip") and commands[1].startswith("cc ")
    (tmp_path / "main.c").write_text(program)
    fmus = str(root / "build" / "fmus") + "/"
    for command in commands[:2]:
        done = subprocess.run(command.replace("build/fmus/", fmus), shell=True, cwd=tmp_path, capture_output=True,
                              text=True, timeout=300)
        assert done.returncode == 0, f"{command}\n{done.stdout}{done.stderr}"
    assert commands[2] == "./controller 1000 > tau_i.txt"
    done = subprocess.run(["./controller", str(STEPS)], cwd=tmp_path, capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    ours = np.array([[float(x) for x in line.split()] for line in done.stdout.splitlines()])
    python = _python_tau_i(built_fmus["controller_maccepa"], STEPS)
    assert ours.shape == (STEPS, 2)
    assert np.array_equal(ours, python)
    assert abs(ours[0, 1] - 3.3667754430880756) < 1e-12 and ours[-1, 1] > ours[0, 1]
