"""Child-process host for tests/test_fmus.py: several instances of each FMU given on the command line,
two from one extraction and one from a second, stepped, terminated and freed. Prints SMOKE OK.

Run first, in a process of its own: should several instances in one process crash (pythonfmu 0.7.0
did without the entry template's fix), the in-process tests report it instead of dying with it."""
import shutil
import sys
import tempfile

from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave


def run(unzipdir, name):
    md = read_model_description(unzipdir)
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzipdir,
                    modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=0.01)
    return fmu


root = tempfile.mkdtemp()
paths = sys.argv[1:]
live = []
for i, path in enumerate(paths):
    unzipdir = extract(path, unzipdir=f"{root}/{i}")
    live += [run(unzipdir, f"first{i}"), run(unzipdir, f"second{i}")]
for fmu in live:
    fmu.doStep(currentCommunicationPoint=0.01, communicationStepSize=0.01)
for fmu in live:
    fmu.terminate()
    fmu.freeInstance()
for i, path in enumerate(paths):
    unzipdir = extract(path, unzipdir=f"{root}/again{i}")
    fmu = run(unzipdir, f"again{i}")
    fmu.terminate()
    fmu.freeInstance()
shutil.rmtree(root, ignore_errors=True)
print("SMOKE OK")
