"""Runs an assembly sequence (API.md: the scene, start, options and steps) as a job: submits it
when compute turns true, then reports its progress each time it runs (attach a Timer to follow
it) and the plans of its maneuvers when it is done."""
import json
import os

import Grasshopper

import cast_gh


class CastAssembly(Grasshopper.Kernel.GH_ScriptInstance):
    def RunScript(self, settings, assembly, compute):
        if isinstance(assembly, str):
            text = assembly
            if os.path.isfile(assembly):
                with open(assembly) as f:
                    text = f.read()
            assembly = json.loads(text)
        client = cast_gh.client(settings)
        key = ghenv.Component.InstanceGuid  # noqa: F821
        if compute:
            try:
                submitted = cast_gh.cached(key, [settings, assembly],
                                           lambda: client.assemble_async(assembly))
            except Exception as error:
                cast_gh.fail(ghenv, error)  # noqa: F821
                return None, None, None, None
        else:
            submitted = cast_gh.last(key)
            if submitted is None:
                cast_gh.remark(ghenv, "set compute to run the assembly")  # noqa: F821
                return None, None, None, None
        job = client.job(submitted["job"])
        progress = job.get("progress") or {}
        done = job["state"] in cast_gh.cast_client.TERMINAL_STATES
        if not done:
            cast_gh.remark(ghenv, "%s: %s, %.0f %%"  # noqa: F821
                           % (job["state"], progress.get("stage", ""),
                              100.0 * (progress.get("fraction") or 0.0)))
            return submitted["assembly"], job["state"], None, None
        result = client.assembly(submitted["assembly"])
        maneuvers = result.get("result", {}).get("maneuvers") or []
        if job["state"] != "succeeded":
            reason = job.get("error") or result.get("result", {}).get("failure")
            cast_gh.fail(ghenv, "assembly %s: %s" % (job["state"], reason))  # noqa: F821
        lines = ["%s / %s: %s" % (m.get("step"), m.get("name"), m.get("status", m.get("kind")))
                 for m in maneuvers]
        plans = [m.get("plan") for m in maneuvers if m.get("plan")]
        return submitted["assembly"], job["state"], lines, plans
