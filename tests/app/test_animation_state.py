"""The animation player without a window: one frame in flight, the frame of now, the last good state kept.

A fake engine (a list of requests) and a fake clock make every step exact.
"""

from __future__ import annotations

import pytest

from app.animation import AnimationPlayer, AnimationState, FrameInfo, FrameMaker, FrameRequest, fields_of
from app.state import AppState
from sss_core.pipeline import Pipeline
from sss_core.scenes.animation import AnimationSpec
from sss_core.settings import SceneSettings


class Clock:
    def __init__(self) -> None:
        self.now = 100.0

    def __call__(self) -> float:
        return self.now


def player_with(fps: float = 24.0, frames: int = 48):  # type: ignore[no-untyped-def]
    scene = AppState(SceneSettings(model="box", resolution=16, shadow_map_resolution=64))
    animation = AnimationState()
    animation.settings.fps = fps
    animation.settings.n_frames = frames
    sent: list[FrameRequest | None] = []
    clock = Clock()

    def submit(request):  # type: ignore[no-untyped-def]
        sent.append(request)
        return len(sent)

    return AnimationPlayer(scene, animation, submit, clock=clock), animation, sent, clock


def done(player, request, ticket, index=0, components=1):  # type: ignore[no-untyped-def]
    player.frame_done(FrameInfo(request, index, "", 48, 24.0, components), ticket)


def test_playing_asks_for_one_frame_at_a_time_and_skips_the_frames_that_fell_due_meanwhile():
    player, animation, sent, clock = player_with()
    animation.settings.playing = True
    assert len(sent) == 1 and sent[0].time_s == 0.0 and animation.settings.active
    clock.now += 0.5  # the frame took half a second: twelve frames at 24 fps fell due meanwhile
    assert len(sent) == 1  # nothing more is asked for while one frame is in flight
    done(player, sent[0], 1)
    assert len(sent) == 2 and sent[1].time_s == pytest.approx(0.5)  # the frame of now, not frame 1
    clock.now += 0.1
    done(player, sent[1], 2)
    assert sent[2].time_s == pytest.approx(0.6) and animation.settings.time_s == pytest.approx(0.5)
    animation.settings.playing = False
    done(player, sent[2], 3)  # the frame in flight when Pause came still shows
    assert len(sent) == 3 and animation.settings.time_s == pytest.approx(0.6)
    assert player.holds_requests is False and player.frame_request() == FrameRequest(sent[2].spec, sent[2].time_s)


def test_while_playing_the_scene_sends_nothing_and_the_next_frame_takes_its_settings():
    player, animation, sent, clock = player_with()
    animation.settings.playing = True
    assert player.holds_requests
    animation.settings.playing = False
    assert not player.holds_requests and player.frame_request() is not None
    animation.settings.active = False
    assert player.frame_request() is None


def test_the_clock_loops_or_stops_at_the_last_frame():
    player, animation, sent, clock = player_with(fps=10.0, frames=10)  # one second a pass
    animation.settings.playing = True
    clock.now += 1.25
    done(player, sent[-1], len(sent))
    assert sent[-1].time_s == pytest.approx(0.25)  # looped
    animation.settings.loop = False
    clock.now += 0.9
    done(player, sent[-1], len(sent))
    assert sent[-1].time_s == pytest.approx(0.9)  # the last frame, and Play ends there
    assert not animation.settings.playing
    done(player, sent[-1], len(sent))
    assert animation.settings.time_s == pytest.approx(0.9)
    animation.settings.playing = True  # Play at the end starts again
    assert sent[-1].time_s == 0.0


def test_scrubbing_asks_for_that_frame_and_while_playing_plays_on_from_it():
    player, animation, sent, clock = player_with()
    animation.settings.time_s = 10 / 24
    assert animation.settings.active and sent[-1].time_s == pytest.approx(10 / 24)
    animation.settings.playing = True
    animation.settings.time_s = 0.25
    assert sent[-1].time_s == pytest.approx(0.25)
    clock.now += 0.1
    done(player, sent[-1], len(sent))
    assert sent[-1].time_s == pytest.approx(0.35)


def test_a_refused_frame_pauses_on_the_last_good_one_with_its_settings():
    player, animation, sent, clock = player_with()
    animation.choose_source("wave")
    animation.settings.time_s = 0.5
    good = sent[-1]
    done(player, good, len(sent))
    animation.choose_source("sequence")  # without a path yet: the frame shown stays, nothing is sent
    assert "needs a path" in animation.message and sent[-1] is good
    assert player.frame_request() == good  # a light move meanwhile relights the frame shown
    animation.settings.path = "/nowhere"
    assert sent[-1].spec.path == "/nowhere" and animation.message == ""
    animation.settings.playing = True
    player.frame_failed("The sequence '/nowhere' does not exist.", sent[-1], len(sent))
    assert animation.message == "The sequence '/nowhere' does not exist."
    assert not animation.settings.playing and animation.settings.active
    assert animation.source == "wave" and animation.settings.time_s == 0.5  # back to what was shown
    assert player.frame_request() == good


def test_with_nothing_good_shown_a_refusal_returns_to_the_still_model():
    player, animation, sent, clock = player_with()
    animation.update(kind="sequence", path="/nowhere")
    animation.settings.playing = True
    player.frame_failed("The sequence '/nowhere' does not exist.", sent[-1], len(sent))
    assert not animation.settings.active and sent[-1] is None  # the still scene is asked for again


def test_a_spec_the_core_refuses_is_never_sent():
    player, animation, sent, clock = player_with()
    player.scene.update_settings(model="buddha")
    animation.settings.playing = True
    assert "Stanford Buddha" in animation.message
    assert [request for request in sent if request is not None] == []
    assert not animation.settings.playing and not animation.settings.active


def test_a_deformer_and_its_amplitude_change_together():
    animation = AnimationState()
    animation.choose_source("twist")
    animation.settings.amplitude = 1.4  # beyond wave's largest (0.25)
    heard = []
    animation.settings.events.deformer.connect(lambda _: heard.append(animation.spec("box")))
    animation.choose_source("wave")
    assert heard[0].deformer == "wave" and heard[0].amplitude == 0.08
    assert fields_of(heard[0])["amplitude"] == 0.08


def test_the_frame_maker_reruns_only_what_changed_for_the_frame_it_holds():
    maker, pipeline = FrameMaker(), Pipeline()
    settings = SceneSettings(model="box", resolution=12, shadow_map_resolution=48)
    spec = AnimationSpec(kind="blobs", n_frames=4, fps=4.0)
    result, info = maker.compute(pipeline, settings, FrameRequest(spec, 0.0))
    assert info.index == 0 and info.components == 2 and "mesh" in result.recomputed
    from dataclasses import replace

    from sss_core.lighting.light import Light

    moved = replace(settings, light=Light(direction=(0.0, 1.0, 0.0)))
    again, _ = maker.compute(pipeline, moved, FrameRequest(spec, 0.0))
    assert again.mesh is result.mesh and not {"mesh", "grid"} & set(again.recomputed)
    together, info = maker.compute(pipeline, moved, FrameRequest(spec, 0.5))
    assert info.index == 2 and info.components == 1 and "mesh" in together.recomputed


def test_opening_another_model_shows_it_unless_a_deformer_moves_it():
    player, animation, sent, clock = player_with()
    animation.settings.time_s = 0.25
    player.scene.update_settings(model="sphere")
    assert animation.settings.active  # the twist now deforms the sphere
    assert player.frame_request().spec.model == "sphere"
    animation.choose_source("blobs")
    player.scene.update_settings(model="torus")
    assert not animation.settings.active and sent[-1] is None  # the still torus is asked for
