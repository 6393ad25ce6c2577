"""A host's Zenoh settings, as launch profiles state them (typed: unknown keys and bad values are
refused). They belong to the bus, which opens sessions from them; the launch profile embeds them."""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class ZenohAuth(_Strict):
    """usrpwd authentication: `user` + `password_env` to present credentials, `dictionary_file`
    (`user:password` lines; `$VARS` expanded) to demand them from connecting sessions."""

    user: str | None = Field(default=None, min_length=1)
    password_env: str | None = Field(
        default=None, min_length=1, description="environment variable holding the password"
    )
    dictionary_file: str | None = Field(
        default=None, description="accepted credentials, for a listening host"
    )

    @model_validator(mode="after")
    def _complete(self) -> ZenohAuth:
        if (self.user is None) != (self.password_env is None):
            raise ValueError("user and password_env go together")
        if self.user is None and self.dictionary_file is None:
            raise ValueError("give user + password_env, dictionary_file, or both")
        return self


class ZenohSettings(_Strict):
    """One host's Zenoh. The supervisor's session uses these settings (a `router` there is the
    host's hub, in-process: no zenohd needed). Nodes use the same settings, or, with
    `node_connect`, run as clients of those endpoints (normally the hub on loopback) with
    `node_auth`. Empty listen/connect with multicast scouting = the embedded default: peers find
    each other on loopback."""

    mode: Literal["peer", "client", "router"] = "peer"
    listen: list[str] = Field(default_factory=list)
    connect: list[str] = Field(default_factory=list)
    multicast_scouting: bool = True
    lease_ms: int = Field(
        default=3000, ge=200, le=60000, description="link lease: a silent peer is dropped after this"
    )
    auth: ZenohAuth | None = None
    access_control: dict | None = Field(default=None, description="Zenoh access_control block, passed as is")
    node_connect: list[str] = Field(
        default_factory=list, description="nodes connect as clients to these endpoints"
    )
    node_auth: ZenohAuth | None = None

    def for_nodes(self) -> ZenohSettings:
        if not self.node_connect:
            return self
        return ZenohSettings(
            mode="client",
            connect=self.node_connect,
            multicast_scouting=False,
            lease_ms=self.lease_ms,
            auth=self.node_auth,
        )
