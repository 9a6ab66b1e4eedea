"""A scene of one assembly step from Rhino or COMPAS meshes: creates it, or adds and removes
objects of an existing one (each change is a new revision on the server)."""
import Grasshopper

import cast_gh


class CastScene(Grasshopper.Kernel.GH_ScriptInstance):
    def RunScript(self, settings, robot, scene_id, ids, meshes, frames, remove, units, update):
        ids = list(ids or [])
        meshes = list(meshes or [])
        frames = list(frames or [])
        if len(ids) != len(meshes) or (frames and len(frames) != len(meshes)):
            cast_gh.fail(ghenv, "ids, meshes and frames (when given) need one item per object")  # noqa: F821
            return None, None, None
        objects = []
        for k, (object_id, mesh) in enumerate(zip(ids, meshes)):
            frame = cast_gh.compas_frame(frames[k]) if frames else None
            objects.append((str(object_id), cast_gh.compas_mesh(mesh), frame))
        inputs = [settings, robot, scene_id, ids, [cast_gh.cast_client.to_data(o[1]) for o in objects],
                  [cast_gh.cast_client.to_data(o[2]) for o in objects], list(remove or []), units]

        def change():
            client = cast_gh.client(settings)
            if not scene_id:
                return client.create_scene(robot or "bar_lab", objects, units=units or None)
            answer = None
            known = set(o["id"] for o in client.scene(scene_id)["objects"])
            new = [o for o in objects if o[0] not in known]
            if new:
                answer = client.add_objects(scene_id, new, units=units or None)
            for object_id in remove or []:
                if object_id in known:
                    answer = client.remove_object(scene_id, object_id)
            return answer or client.scene(scene_id)

        if not update:
            answer = cast_gh.last(ghenv.Component.InstanceGuid)  # noqa: F821
            if answer is None:
                cast_gh.remark(ghenv, "set update to send the scene")  # noqa: F821
                return None, None, None
        else:
            try:
                answer = cast_gh.cached(ghenv.Component.InstanceGuid, inputs, change)  # noqa: F821
            except Exception as error:
                cast_gh.fail(ghenv, error)  # noqa: F821
                return None, None, None
        for warning in answer.get("warnings") or []:
            cast_gh.warn(ghenv, warning)  # noqa: F821
        return answer["id"], answer["revision"], [o["id"] for o in answer["objects"]]
