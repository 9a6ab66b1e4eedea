"""The plan as compas_rrc instructions for both robots, sent with its sync points kept when
send is true and a compas_rrc AbbClient per robot is connected."""
import Grasshopper

import cast_gh


class CastRRCSend(Grasshopper.Kernel.GH_ScriptInstance):
    def RunScript(self, settings, plan_id, rate_hz, abb_robot1, abb_robot2, send):
        if not plan_id:
            cast_gh.remark(ghenv, "connect a plan id")  # noqa: F821
            return None, None, None, None
        client = cast_gh.client(settings)
        try:
            body = cast_gh.cached(("rrc", plan_id), [settings, rate_hz],
                                  lambda: client.trajectory(plan_id, format="rrc",
                                                            rate_hz=rate_hz or None))
        except Exception as error:
            cast_gh.fail(ghenv, error)  # noqa: F821
            return None, None, None, None
        robot1 = cast_gh.cast_client.rrc_instructions(body, "robot1")
        robot2 = cast_gh.cast_client.rrc_instructions(body, "robot2")
        sync = ["%s: robot1 #%d, robot2 #%d" % (p["name"], p["instructions"]["robot1"],
                                                p["instructions"]["robot2"])
                for p in body.get("sync") or []]
        sent = None
        if send:
            if abb_robot1 is None or abb_robot2 is None:
                cast_gh.fail(ghenv, "connect a compas_rrc AbbClient for each robot to send")  # noqa: F821
            else:
                try:
                    counts = cast_gh.cached(
                        ghenv.Component.InstanceGuid, [plan_id, rate_hz],  # noqa: F821
                        lambda: cast_gh.cast_client.rrc_send(
                            body, {"robot1": abb_robot1, "robot2": abb_robot2}))
                    sent = [counts["robot1"], counts["robot2"]]
                except Exception as error:
                    cast_gh.fail(ghenv, error)  # noqa: F821
        return robot1, robot2, sync, sent
