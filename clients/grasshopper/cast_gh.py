"""What CAST's Grasshopper components share (Rhino 8, CPython).

The components in components/ are thin: they turn Rhino or COMPAS inputs into calls of the
Python client (clients/python/cast_client.py) and its answers into geometry to draw. This module
holds the common parts: the client of the Settings component, results cached per component
(Grasshopper re-runs a component on every input change; a plan must not be re-planned because a
slider moved), messages on the component (its balloon; red for errors), and the conversions
between Rhino and COMPAS geometry (compas_rhino, which ships with COMPAS for Rhino).

Install: put this folder and clients/python on Rhino's Python path (docs: README.md here).
"""

import json

import cast_client

__all__ = ["settings", "client", "cached", "remark", "warn", "fail", "compas_mesh", "compas_frame",
           "rhino_mesh", "rhino_polyline", "rhino_plane"]

# The key prefix in scriptcontext.sticky (Grasshopper's document-wide dict).
_STICKY = "cast_gh:"


def _sticky():
    import scriptcontext
    return scriptcontext.sticky


def _message(ghenv, level, text):
    import Grasshopper
    levels = Grasshopper.Kernel.GH_RuntimeMessageLevel
    ghenv.Component.AddRuntimeMessage(getattr(levels, level), text)


def remark(ghenv, text):
    """A grey note on the component."""
    _message(ghenv, "Remark", text)


def warn(ghenv, text):
    """An orange warning on the component."""
    _message(ghenv, "Warning", text)


def fail(ghenv, error):
    """Turns the component red with the server's message (CastError) or the exception's."""
    if isinstance(error, cast_client.CastError):
        where = " at %s" % error.path if getattr(error, "path", None) else ""
        text = "%s%s: %s" % (error.name or error.status, where, error.message)
    else:
        text = str(error)
    _message(ghenv, "Error", text)
    return text


def settings(url=None, token=None, timeout=None):
    """The Settings component's output: what every other component connects to."""
    return {"url": url or cast_client.DEFAULT_URL, "token": token or None,
            "timeout": float(timeout) if timeout else cast_client.DEFAULT_TIMEOUT_S}


def client(config):
    """The client of a Settings output (a default one when nothing is connected)."""
    config = config or settings()
    return cast_client.CastClient(config["url"], token=config.get("token"),
                                  timeout=config.get("timeout") or cast_client.DEFAULT_TIMEOUT_S)


def cached(component_id, inputs, compute):
    """compute() once per distinct `inputs` (JSON-serializable) of one component instance; the
    last result is returned while the inputs stay the same."""
    sticky = _sticky()
    key = _STICKY + str(component_id)
    fingerprint = json.dumps(inputs, sort_keys=True, default=str)
    entry = sticky.get(key)
    if entry is not None and entry[0] == fingerprint:
        return entry[1]
    result = compute()
    sticky[key] = (fingerprint, result)
    return result


def last(component_id):
    """The last cached result of a component instance, or None."""
    entry = _sticky().get(_STICKY + str(component_id))
    return None if entry is None else entry[1]


# -- geometry ---------------------------------------------------------------------------------

def _is_compas(value):
    return hasattr(value, "__data__") or hasattr(value, "to_data")


def compas_mesh(value):
    """A COMPAS Mesh or Box as it is; a Rhino mesh through compas_rhino."""
    if _is_compas(value):
        return value
    from compas_rhino.conversions import mesh_to_compas
    return mesh_to_compas(value)


def compas_frame(value):
    """A COMPAS Frame or Transformation as it is; a Rhino Plane through compas_rhino."""
    if value is None or _is_compas(value):
        return value
    from compas_rhino.conversions import plane_to_compas_frame
    return plane_to_compas_frame(value)


def rhino_mesh(mesh):
    from compas_rhino.conversions import mesh_to_rhino
    return mesh_to_rhino(mesh)


def rhino_polyline(points):
    from compas.geometry import Polyline
    from compas_rhino.conversions import polyline_to_rhino
    return polyline_to_rhino(Polyline(points))


def rhino_plane(frame):
    from compas_rhino.conversions import frame_to_rhino_plane
    return frame_to_rhino_plane(frame)


def frame_from_json(frame):
    """A COMPAS Frame from the server's {"point", "xaxis", "yaxis"}."""
    from compas.geometry import Frame
    return Frame(frame["point"], frame["xaxis"], frame["yaxis"])


def transformation_from_json(matrix):
    """A COMPAS Transformation from the server's 4 x 4 row-major "matrix"."""
    from compas.geometry import Transformation
    return Transformation.from_matrix(matrix)
