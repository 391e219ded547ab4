"""Farmer API: routes, tasks (create through dispatch, cancel), Stop all and Release all."""

from django.shortcuts import get_object_or_404
from drf_spectacular.utils import extend_schema, extend_schema_view
from rest_framework import mixins, status, viewsets
from rest_framework.decorators import action, api_view
from rest_framework.exceptions import NotFound
from rest_framework.permissions import IsAuthenticated
from rest_framework.response import Response

from fleet.models import CAN_COMMAND
from fleet.permissions import FarmRole, farms_of, require_command
from fleet.query import choice_param, farm_param, filter_parameters, flag_param, id_param
from tasks import services
from tasks.models import Purpose, Route, State, Task
from tasks.serializers import (
    CommandSerializer,
    FlagSerializer,
    ReleaseAllSerializer,
    RouteSerializer,
    StopAllSerializer,
    TaskSerializer,
)
from vehicles.commands import Command
from vehicles.models import Vehicle


@extend_schema_view(
    list=extend_schema(parameters=filter_parameters(farm="slug", purpose=Purpose.values))
)
class RouteViewSet(
    mixins.ListModelMixin,
    mixins.RetrieveModelMixin,
    mixins.DestroyModelMixin,
    viewsets.GenericViewSet,
):
    serializer_class = RouteSerializer
    permission_classes = [IsAuthenticated, FarmRole]
    write_roles = CAN_COMMAND

    def get_queryset(self):
        routes = Route.objects.filter(farm__in=farms_of(self.request.user)).select_related("farm")
        farm = farm_param(self.request)
        purpose = choice_param(self.request, "purpose", Purpose.values)
        if farm:
            routes = routes.filter(farm__slug=farm)
        return routes.filter(purpose=purpose) if purpose else routes

    @staticmethod
    def farm_id_of(obj) -> int:
        return obj.farm_id


@extend_schema_view(
    list=extend_schema(
        parameters=filter_parameters(farm="slug", vehicle="id", state=State.values, open="flag")
    )
)
class TaskViewSet(mixins.ListModelMixin, mixins.RetrieveModelMixin, viewsets.GenericViewSet):
    serializer_class = TaskSerializer

    def get_queryset(self):
        tasks = (
            Task.objects.filter(vehicle__farm__in=farms_of(self.request.user))
            .select_related("vehicle", "created_by")
            .prefetch_related("history__by")
        )
        request = self.request
        for lookup, value in (
            ("vehicle__farm__slug", farm_param(request)),
            ("vehicle_id", id_param(request, "vehicle")),
            ("state", choice_param(request, "state", State.values)),
        ):
            if value is not None:
                tasks = tasks.filter(**{lookup: value})
        if flag_param(request, "open"):
            tasks = tasks.open()
        return tasks

    @extend_schema(request=CommandSerializer, responses={201: TaskSerializer, 200: FlagSerializer})
    def create(self, request):
        """Give a vehicle a command (Table 1 of the paper). Stop and Release (which lifts
        a Stop without a task) answer 200 with no task; Release of a vehicle that is not
        stopped is a 400. A task for an offline vehicle is a 400 naming `when_offline`
        unless it says "wait"."""
        command = CommandSerializer(data=request.data)
        command.is_valid(raise_exception=True)
        data = command.validated_data
        vehicle = Vehicle.objects.filter(
            farm__in=farms_of(request.user), pk=data["vehicle"]
        ).first()
        if vehicle is None:
            raise NotFound("no such vehicle")
        require_command(request.user, vehicle.farm_id)
        task = services.dispatch(
            vehicle=vehicle,
            kind=data["kind"],
            params=data["params"],
            by=request.user,
            queue=data["queue"],
            when_offline=data["when_offline"],
        )
        if task is None:
            flag = "released" if data["kind"] == Command.RELEASE else "stopped"
            return Response({flag: 1}, status=status.HTTP_200_OK)
        return Response(TaskSerializer(task).data, status=status.HTTP_201_CREATED)

    @extend_schema(request=None, responses={200: TaskSerializer})
    @action(detail=True, methods=["post"])
    def cancel(self, request, pk=None):
        task = self.get_object()
        require_command(request.user, task.vehicle.farm_id)
        services.cancel(task=task, by=request.user)
        return Response(TaskSerializer(task).data)


@extend_schema(request=None, responses={200: StopAllSerializer})
@api_view(["POST"])
def stop_all(request, slug: str):
    """Stop every vehicle of the farm at once."""
    farm = get_object_or_404(farms_of(request.user), slug=slug)
    require_command(request.user, farm.pk)
    stopped = services.stop_all(farm=farm, by=request.user)
    return Response({"stopped": stopped})


@extend_schema(request=None, responses={200: ReleaseAllSerializer})
@api_view(["POST"])
def release_all(request, slug: str):
    """Lift every Stop on the farm (after a Stop all); the vehicles stay still until
    they are given a task. A 400 when no vehicle is stopped."""
    farm = get_object_or_404(farms_of(request.user), slug=slug)
    require_command(request.user, farm.pk)
    released = services.release_all(farm=farm, by=request.user)
    return Response({"released": released})
