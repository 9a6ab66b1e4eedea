"""Where the CAST components find cast-server: its URL and token; checks it when asked."""
import Grasshopper

import cast_gh


class CastSettings(Grasshopper.Kernel.GH_ScriptInstance):
    def RunScript(self, url, token, check):
        config = cast_gh.settings(url, token)
        health = None
        if check:
            try:
                health = cast_gh.client(config).health()
                cast_gh.remark(ghenv, "cast-server %s at %s, up %.0f s"  # noqa: F821 (ghenv)
                               % (health["version"], config["url"], health["uptime_s"]))
            except Exception as error:
                cast_gh.fail(ghenv, error)  # noqa: F821
        return config, health
