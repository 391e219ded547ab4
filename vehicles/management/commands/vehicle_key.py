"""Create a key for a vehicle's computer and print it alone (for provisioning scripts)."""

from django.core.management.base import BaseCommand, CommandError

from vehicles.models import Vehicle, VehicleKey


class Command(BaseCommand):
    help = "Create a new key for a vehicle and print it alone on standard output."

    def add_arguments(self, parser):
        parser.add_argument("--farm", required=True, help="The farm's slug")
        parser.add_argument("--vehicle", required=True, help="The vehicle's name")
        parser.add_argument("--label", default="vehicle_key command")

    def handle(self, *args, farm: str, vehicle: str, label: str, **options):
        found = Vehicle.objects.filter(farm__slug=farm, name=vehicle).first()
        if found is None:
            raise CommandError(f"no vehicle named {vehicle!r} on farm {farm!r}")
        _, secret = VehicleKey.issue(found, label=label)
        self.stdout.write(secret)
