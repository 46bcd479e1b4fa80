"""modelDescription.xml of a native FMU (FMI 2.0 co-simulation), from the plain-data
interface of :mod:`.interface`. Value references follow the order that
native/fmi2_kernel.c gives them: the three solver parameters, the inputs, the outputs."""

from __future__ import annotations

from datetime import datetime, timezone
from xml.etree.ElementTree import Element, SubElement, indent, tostring

from .interface import BASE_UNITS


def model_description(spec: dict, *, name: str, ident: str, guid: str, sources: list,
                      stop_time: float, step_size: float, version: str) -> bytes:
    root = Element("fmiModelDescription", {
        "fmiVersion": "2.0", "modelName": name, "guid": guid, "description": spec["description"],
        "generationTool": f"flexfmu {version}", "variableNamingConvention": "flat",
        "numberOfEventIndicators": "0",
        "generationDateAndTime": datetime.now(timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")})
    cs = SubElement(root, "CoSimulation", {
        "modelIdentifier": ident, "needsExecutionTool": "false",
        "canHandleVariableCommunicationStepSize": "true", "canInterpolateInputs": "false",
        "maxOutputDerivativeOrder": "0", "canRunAsynchronuously": "false",
        "canBeInstantiatedOnlyOncePerProcess": "false", "canNotUseMemoryManagementFunctions": "true",
        "canGetAndSetFMUstate": "true", "canSerializeFMUstate": "true",
        "providesDirectionalDerivative": "false"})
    files = SubElement(cs, "SourceFiles")
    for source in sources:
        SubElement(files, "File", name=source)
    variables = [(v, "parameter") for v in spec["parameters"]] + \
        [(v, "input") for v in spec["inputs"]] + [(v, "output") for v in spec["outputs"]]
    units = sorted({v["unit"] for v, _ in variables if v.get("unit")})
    definitions = SubElement(root, "UnitDefinitions")
    for unit in units:
        SubElement(SubElement(definitions, "Unit", name=unit), "BaseUnit",
                   {k: str(e) for k, e in BASE_UNITS[unit].items()})
    SubElement(root, "DefaultExperiment", startTime="0.0", stopTime=repr(float(stop_time)),
               stepSize=repr(float(step_size)))
    model = SubElement(root, "ModelVariables")
    outputs = []
    for reference, (v, causality) in enumerate(variables):
        attributes = {"name": v["name"], "valueReference": str(reference),
                      "description": v["description"], "causality": causality,
                      "variability": "fixed" if causality == "parameter" else "continuous"}
        if causality == "parameter":
            attributes["initial"] = "exact"
        real = {} if causality == "output" else {"start": repr(float(v["start"]))}
        if v.get("unit"):
            real["unit"] = v["unit"]
        SubElement(SubElement(model, "ScalarVariable", attributes), "Real", real)
        if causality == "output":
            outputs.append(str(reference + 1))
    structure = SubElement(root, "ModelStructure")
    # outputs are functions of the state only: no direct feedthrough from the inputs
    for tag in ("Outputs", "InitialUnknowns"):
        group = SubElement(structure, tag)
        for index in outputs:
            SubElement(group, "Unknown", index=index, dependencies="")
    indent(root)
    return b'<?xml version="1.0" encoding="UTF-8"?>\n' + tostring(root, encoding="utf-8") + b"\n"
