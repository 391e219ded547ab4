"""What the farmer API shows of routes and tasks, and what a command must carry."""

from rest_framework import serializers

from fleet.serializers import storable_json
from tasks.models import Route, Task, TaskEvent
from vehicles.commands import Command


class RouteSerializer(serializers.ModelSerializer):
    farm: serializers.SlugRelatedField = serializers.SlugRelatedField(
        slug_field="slug", read_only=True
    )
    waypoint_count = serializers.IntegerField(read_only=True)

    class Meta:
        model = Route
        fields = [
            "id",
            "farm",
            "name",
            "purpose",
            "field",
            "points",
            "speeds",
            "length_m",
            "waypoint_count",
            "source_name",
            "source_format",
            "created_at",
        ]
        read_only_fields = fields


class TaskEventSerializer(serializers.ModelSerializer):
    # null: the vehicle or the server
    by: serializers.StringRelatedField = serializers.StringRelatedField(allow_null=True)

    class Meta:
        model = TaskEvent
        fields = ["from_state", "to_state", "at", "by", "reason"]


class TaskSerializer(serializers.ModelSerializer):
    vehicle_name = serializers.CharField(source="vehicle.name", read_only=True)
    created_by: serializers.StringRelatedField = serializers.StringRelatedField(allow_null=True)
    history = TaskEventSerializer(many=True, read_only=True)

    class Meta:
        model = Task
        fields = [
            "id",
            "vehicle",
            "vehicle_name",
            "kind",
            "params",
            "route",
            "field",
            "leader",
            "station",
            "state",
            "revision",
            "progress",
            "message",
            "created_by",
            "created_at",
            "sent_at",
            "started_at",
            "finished_at",
            "expires_at",
            "history",
        ]
        read_only_fields = fields


class CommandSerializer(serializers.Serializer):
    """A farmer's command: which vehicle, what to do, and that command's parameters."""

    vehicle = serializers.IntegerField()
    kind = serializers.ChoiceField(choices=Command.choices)
    params = serializers.DictField(required=False, default=dict, validators=[storable_json])
    queue = serializers.BooleanField(
        required=False,
        default=False,
        help_text="Run after the current task instead of replacing it",
    )
    when_offline = serializers.ChoiceField(
        choices=["wait"],
        required=False,
        allow_null=True,
        default=None,
        help_text=(
            'A command for an offline vehicle is refused unless this is "wait": then it'
            " waits OFFLINE_COMMAND_WAIT seconds (default 60) for the vehicle to come back"
            " and expires if it does not. Stop and Release never wait: they are flags."
        ),
    )


class FlagSerializer(serializers.Serializer):
    """The answer to Stop and Release, which change a flag and make no task."""

    stopped = serializers.IntegerField(required=False, help_text="1 for a Stop")
    released = serializers.IntegerField(required=False, help_text="1 for a Release")


class StopAllSerializer(serializers.Serializer):
    stopped = serializers.IntegerField()


class ReleaseAllSerializer(serializers.Serializer):
    released = serializers.IntegerField()


class CoverageSerializer(serializers.Serializer):
    """A coverage plan's options: in a preview (tasks/uploads.py) and as a job."""

    working_width_m = serializers.FloatField(min_value=0.5, max_value=100)
    min_turn_radius_m = serializers.FloatField(default=0.0, min_value=0, max_value=100)
    headland_m = serializers.FloatField(
        required=False, min_value=0, max_value=200, help_text="default: the field's own"
    )
    angle_deg = serializers.FloatField(
        required=False,
        allow_null=True,
        min_value=0,
        max_value=180,
        help_text="swath bearing; default: the angle with the fewest turns",
    )
    followers = serializers.IntegerField(default=0, min_value=0, max_value=10)
    name = serializers.CharField(required=False, max_length=100)
    preview = serializers.BooleanField(default=False)
